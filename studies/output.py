"""Safe outputs: never lose a user's file, never leave a half-written one.

Directories (``reproduce``, ``atlas``): :func:`prepare_output` checks, before
any computing, that the output can be written; :func:`staged_output` then
yields a staging directory inside it and, on success, moves the new files in
one by one (``os.replace``, Ctrl-C deferred meanwhile) and records them in a
manifest, :data:`MANIFEST`. A re-run replaces only the files the manifest
lists, and only with ``overwrite``; any other file in the directory makes it
refuse. A symlinked output directory is followed (files go into its target).
New directories get the user's umask.

Concurrent runs. The commit is exclusive: it holds a claim, the file
:data:`CLAIM` created with ``O_CREAT | O_EXCL`` (holding the run's process
id) and removed when the commit ends; a claim whose process no longer exists
is stale and taken over. A run that finds the claim held refuses ("another
pvhosting run is writing there"), and so does a run without ``overwrite``
whose directory received another run's output since it started (each
manifest carries a unique run id): nothing of either is mixed or lost.

Single files (``sweep``, ``simulate``): :func:`check_output_file` before the
computing, :func:`atomic_file` to write (temporary file beside the target,
then ``os.replace``; a symlink is followed, never replaced).

Every message names the user's path, never a temporary one.
"""

from __future__ import annotations

import contextlib
import json
import os
import secrets
import shutil
import signal
import threading
from pathlib import Path
from impedance.errors import PVHostingError

__all__ = ["MANIFEST", "CLAIM", "prepare_output", "staged_output", "check_output_file",
           "atomic_file"]

MANIFEST = ".pvhosting-manifest.json"
CLAIM = ".pvhosting-claim"
_STAGING = ".pvhosting-staging-"


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _show(path) -> str:
    return repr(str(path))


def _writable_dir(d: Path, what: str, user: Path) -> None:
    if not d.is_dir():
        raise PVHostingError(f"{what} {_show(user)}: directory {_show(d)} does not exist")
    if not os.access(d, os.W_OK | os.X_OK):
        raise PVHostingError(f"{what} {_show(user)}: directory {_show(d)} is not writable")


def _read_manifest(out: Path) -> list[str] | None:
    path = out / MANIFEST
    if not path.is_file() or path.is_symlink():
        return None
    try:
        files = json.loads(path.read_text())["files"]
    except (OSError, ValueError, KeyError, TypeError):
        return None
    if not isinstance(files, list) or not all(isinstance(f, str) for f in files):
        return None
    return [f for f in files if f and not Path(f).is_absolute() and ".." not in Path(f).parts]


def _foreign(out: Path, ours: set[str]) -> list[str]:
    """Entries of ``out`` (recursively) that pvhosting did not write: anything
    but the manifest's regular files, the manifest itself and staging dirs;
    directories count only through their contents."""
    found = []
    for root, dirs, files in os.walk(out):
        rel_root = Path(root).relative_to(out)
        for name in list(dirs):
            full = Path(root) / name
            if rel_root == Path(".") and name.startswith(_STAGING):
                dirs.remove(name)
            elif full.is_symlink():
                found.append((rel_root / name).as_posix())
                dirs.remove(name)
        for name in files:
            rel = (rel_root / name).as_posix()
            if rel in (MANIFEST, CLAIM) and rel_root == Path("."):
                continue
            full = Path(root) / name
            if rel not in ours or full.is_symlink():
                found.append(rel)
    return sorted(found)


def _refuse_foreign(user: Path, foreign: list[str]) -> None:
    shown = ", ".join(foreign[:5]) + (f" and {len(foreign) - 5} more" if len(foreign) > 5 else "")
    raise PVHostingError(f"output {_show(user)} holds files pvhosting did not write ({shown}); "
                     "move them or choose another --output")


def prepare_output(path, overwrite: bool = False) -> Path:
    """Check that directory ``path`` can receive an output; return it as a Path.

    Call it before computing. ``path`` may not exist yet (its parent must be a
    writable directory), may be an empty directory, or, with ``overwrite``, a
    directory holding only files of an earlier pvhosting output (its
    manifest). A symlink to a directory is followed. Anything else is a
    ``ValueError`` naming ``path``.
    """
    user = Path(path)
    out = user.resolve() if user.is_symlink() else user
    if user.is_symlink() and not out.exists():
        raise PVHostingError(f"output {_show(user)} is a symlink to {_show(out)}, which does not exist")
    if not out.exists():
        _writable_dir(out.absolute().parent, "output", user)
        return user
    if not out.is_dir():
        raise PVHostingError(f"output {_show(user)} exists and is not a directory")
    _writable_dir(out, "output", user)
    if not any(e for e in out.iterdir() if not e.name.startswith(_STAGING) and e.name != CLAIM):
        return user
    ours = _read_manifest(out)
    if ours is None:
        raise PVHostingError(f"output {_show(user)} is a non-empty directory not written by "
                         "pvhosting (no manifest); choose another --output")
    foreign = _foreign(out, set(ours))
    if foreign:
        _refuse_foreign(user, foreign)
    if not overwrite:
        raise PVHostingError(f"output {_show(user)} holds an earlier pvhosting output; pass "
                         "--overwrite to replace it")
    return user


@contextlib.contextmanager
def _sigint_deferred():
    """Hold Ctrl-C (SIGINT) back for the duration of the block."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})


def _commit(stage: Path, out: Path, user: Path, writer: str, old: list[str]) -> None:
    new = sorted(p.relative_to(stage).as_posix() for p in stage.rglob("*")
                 if p.is_file() and not p.is_symlink())
    foreign = _foreign(out, set(old))        # again: files may have appeared meanwhile
    if foreign:
        _refuse_foreign(user, foreign)
    with _sigint_deferred():
        mask = _umask()
        for rel in new:
            target = out / rel
            for parent in reversed(target.relative_to(out).parents[:-1]):
                d = out / parent
                if not d.is_dir():
                    d.mkdir()
                    d.chmod(0o777 & ~mask)
            os.replace(stage / rel, target)
        for rel in sorted(set(old) - set(new)):
            (out / rel).unlink(missing_ok=True)
            for parent in (out / rel).relative_to(out).parents[:-1]:
                with contextlib.suppress(OSError):
                    (out / parent).rmdir()      # only if empty
        manifest = {"written_by": f"pvhosting {writer}", "run": secrets.token_hex(8),
                    "files": new}
        tmp = out / f".{MANIFEST}.{secrets.token_hex(4)}.tmp"
        tmp.write_text(json.dumps(manifest, indent=1) + "\n")
        os.replace(tmp, out / MANIFEST)
        shutil.rmtree(stage, ignore_errors=True)


def _manifest_text(out: Path) -> str | None:
    """The manifest as it is now (None if there is none): which run wrote last."""
    try:
        return (out / MANIFEST).read_text()
    except (OSError, UnicodeDecodeError):
        return None


def _claim_owner(path: Path) -> int | None:
    """Process id recorded in a claim, or None if it cannot be read (yet)."""
    try:
        return int(path.read_text().strip())
    except (OSError, ValueError):
        return None


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


@contextlib.contextmanager
def _claimed(out: Path, user: Path):
    """Hold the output's claim (module docstring) for the block, or refuse."""
    path = out / CLAIM
    for attempt in range(2):
        try:
            fd = os.open(path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
            break
        except FileExistsError:
            owner = _claim_owner(path)
            if attempt == 0 and owner is not None and not _alive(owner):
                path.unlink(missing_ok=True)            # stale: its run no longer exists
                continue
            who = f" (process {owner})" if owner is not None else ""
            raise PVHostingError(f"output {_show(user)}: another pvhosting run{who} is writing there; "
                             "nothing was written, run again when it has finished") from None
    try:
        os.write(fd, f"{os.getpid()}\n".encode())
        os.close(fd)
        yield
    finally:
        path.unlink(missing_ok=True)


@contextlib.contextmanager
def staged_output(out, writer: str, overwrite: bool = False):
    """Yield an empty staging directory; on success its files replace the
    output's (see the module docstring); on any error, or Ctrl-C, nothing in
    ``out`` changes and the staging directory is removed.

    Parameters
    ----------
    out : str or Path
        The output directory, as the user named it (checked again here with
        :func:`prepare_output`).
    writer : str
        Sub-command name, recorded in the manifest.
    overwrite : bool, default False
        Replace an earlier pvhosting output.
    """
    user = Path(out)
    prepare_output(user, overwrite)
    real = user.resolve()
    before = _manifest_text(real)
    created = not real.exists()
    mask = _umask()
    try:
        if created:
            try:
                real.mkdir()
                real.chmod(0o777 & ~mask)
            except FileExistsError:             # another run made it meanwhile
                created = False
        stage = real / f"{_STAGING}{secrets.token_hex(6)}"
        stage.mkdir()
    except OSError as exc:
        if created:
            with contextlib.suppress(OSError):
                real.rmdir()
        raise PVHostingError(f"output {_show(user)} cannot be created ({exc.strerror})") from None
    try:
        yield stage
        with _claimed(real, user):
            if not overwrite and _manifest_text(real) != before:
                raise PVHostingError(f"output {_show(user)}: another pvhosting run has written there "
                                 "since this one started; its files are kept and nothing was "
                                 "written (pass --overwrite to replace them)")
            _commit(stage, real, user, writer, _read_manifest(real) or [])
    except BaseException as exc:
        shutil.rmtree(stage, ignore_errors=True)
        if created:
            with contextlib.suppress(OSError):
                real.rmdir()                    # only if still empty
        if isinstance(exc, OSError):
            raise PVHostingError(f"output {_show(user)}: writing failed "
                             f"({exc.strerror or type(exc).__name__})") from None
        raise


def check_output_file(path, overwrite: bool = False, what: str = "output") -> Path:
    """Check, before computing, that file ``path`` can be written; return the
    real target (a symlink is followed). ``ValueError`` naming ``path`` if it
    exists (without ``overwrite``), is a directory, or its directory is missing
    or not writable."""
    user = Path(path)
    target = user.resolve() if user.is_symlink() else user
    if target.is_dir():
        raise PVHostingError(f"{what} {_show(user)} is a directory; name a file")
    if target.exists() and not overwrite:
        raise PVHostingError(f"{what} {_show(user)} exists; pass --overwrite to replace it")
    if target.exists() and not os.access(target, os.W_OK):
        raise PVHostingError(f"{what} {_show(user)} is not writable")
    _writable_dir(target.absolute().parent, what, user)
    return target


@contextlib.contextmanager
def atomic_file(path, overwrite: bool = False, what: str = "output"):
    """Yield a temporary path beside ``path`` (same suffix) to write; on success
    it replaces ``path`` (mode 0o666 less the umask); on error it is removed."""
    user = Path(path)
    target = check_output_file(user, overwrite, what)
    tmp = target.with_name(f".{target.stem}.{secrets.token_hex(6)}.tmp{target.suffix}")
    try:
        yield tmp
        if not tmp.exists():
            raise PVHostingError(f"{what} {_show(user)}: nothing was written")
        tmp.chmod(0o666 & ~_umask())
        if not overwrite and target.exists():
            raise PVHostingError(f"{what} {_show(user)} appeared meanwhile; pass --overwrite "
                             "to replace it")
        os.replace(tmp, target)
    except OSError as exc:
        raise PVHostingError(f"{what} {_show(user)}: writing failed "
                         f"({exc.strerror or type(exc).__name__})") from None
    finally:
        tmp.unlink(missing_ok=True)
