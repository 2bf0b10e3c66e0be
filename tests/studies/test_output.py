"""Output safety: never delete a user's file, never leave a half-written one."""

import json
import os
import stat

import pytest

from studies.output import (MANIFEST, atomic_file, check_output_file, prepare_output,
                            staged_output)


def _write(out, files, writer="test", overwrite=False):
    with staged_output(out, writer, overwrite) as stage:
        for name, text in files.items():
            (stage / name).parent.mkdir(parents=True, exist_ok=True)
            (stage / name).write_text(text)


def _entries(d):
    return sorted(p.relative_to(d).as_posix() for p in d.rglob("*"))


def test_new_directory_has_files_manifest_and_umask(tmp_path):
    out = tmp_path / "res"
    old = os.umask(0o027)
    try:
        _write(out, {"report.md": "r", "archives/a.nc": "a"})
    finally:
        os.umask(old)
    assert _entries(out) == [MANIFEST, "archives", "archives/a.nc", "report.md"]
    assert json.loads((out / MANIFEST).read_text())["files"] == ["archives/a.nc", "report.md"]
    assert stat.S_IMODE(out.stat().st_mode) == 0o750            # 0o777 & ~umask, not 0o700
    assert stat.S_IMODE((out / "archives").stat().st_mode) == 0o750
    assert _entries(tmp_path) == ["res"] + [f"res/{e}" for e in _entries(out)]


def test_rerun_refuses_without_overwrite_and_replaces_only_own_files(tmp_path):
    out = tmp_path / "res"
    _write(out, {"report.md": "old", "stale.csv": "old"})
    with pytest.raises(ValueError, match="earlier pvhosting output; pass --overwrite"):
        prepare_output(out)
    _write(out, {"report.md": "new"}, overwrite=True)
    assert (out / "report.md").read_text() == "new"
    assert not (out / "stale.csv").exists()                   # ours, no longer written
    assert _entries(out) == [MANIFEST, "report.md"]


def test_user_file_is_never_deleted(tmp_path):
    out = tmp_path / "res"
    _write(out, {"report.md": "old"})
    (out / "notes.txt").write_text("precious")
    with pytest.raises(ValueError, match=r"holds files pvhosting did not write \(notes.txt\)"):
        prepare_output(out, overwrite=True)
    with pytest.raises(ValueError, match="notes.txt"):
        _write(out, {"report.md": "new"}, overwrite=True)
    assert (out / "notes.txt").read_text() == "precious"
    assert (out / "report.md").read_text() == "old"
    assert _entries(out) == [MANIFEST, "notes.txt", "report.md"]


def test_file_appearing_during_the_run_is_kept(tmp_path):
    out = tmp_path / "res"
    _write(out, {"report.md": "old"})
    with pytest.raises(ValueError, match="mine.txt"):
        with staged_output(out, "test", overwrite=True) as stage:
            (stage / "report.md").write_text("new")
            (out / "mine.txt").write_text("precious")
    assert (out / "mine.txt").read_text() == "precious"
    assert (out / "report.md").read_text() == "old"
    assert _entries(out) == [MANIFEST, "mine.txt", "report.md"]


def test_foreign_directory_refused(tmp_path):
    (tmp_path / "mine.txt").write_text("precious")
    with pytest.raises(ValueError, match="not written by pvhosting"):
        prepare_output(tmp_path, overwrite=True)


def test_empty_existing_directory_is_accepted(tmp_path):
    out = tmp_path / "res"
    out.mkdir()
    _write(out, {"report.md": "r"})
    assert (out / "report.md").read_text() == "r"


def test_error_and_interrupt_leave_nothing(tmp_path):
    out = tmp_path / "res"
    for exc in (RuntimeError("boom"), KeyboardInterrupt()):
        with pytest.raises(type(exc)):
            with staged_output(out, "test") as stage:
                (stage / "report.md").write_text("half")
                raise exc
        assert list(tmp_path.iterdir()) == []                 # no res/, no staging, no .old
    _write(out, {"report.md": "old"})
    with pytest.raises(KeyboardInterrupt):
        with staged_output(out, "test", overwrite=True) as stage:
            (stage / "report.md").write_text("half")
            raise KeyboardInterrupt
    assert _entries(out) == [MANIFEST, "report.md"] and (out / "report.md").read_text() == "old"


def test_symlinked_output_is_followed_not_replaced(tmp_path):
    real = tmp_path / "real"
    real.mkdir()
    link = tmp_path / "link"
    link.symlink_to(real)
    _write(link, {"report.md": "r"})
    _write(link, {"report.md": "r2"}, overwrite=True)
    assert link.is_symlink() and (real / "report.md").read_text() == "r2"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["link", "real"]
    dangling = tmp_path / "dangling"
    dangling.symlink_to(tmp_path / "nowhere")
    with pytest.raises(ValueError, match="is a symlink to .* which does not exist"):
        prepare_output(dangling)


def test_unwritable_or_missing_parent(tmp_path):
    with pytest.raises(ValueError, match=r"output '.*/no/res': directory '.*/no' does not exist"):
        prepare_output(tmp_path / "no" / "res")
    (tmp_path / "file").write_text("x")
    with pytest.raises(ValueError, match="exists and is not a directory"):
        prepare_output(tmp_path / "file")
    if os.geteuid() != 0:                                      # root writes anywhere
        ro = tmp_path / "ro"
        ro.mkdir(mode=0o555)
        with pytest.raises(ValueError, match="is not writable"):
            prepare_output(ro / "res")


def test_output_dot_with_other_files_refused(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "project.py").write_text("x")
    with pytest.raises(ValueError, match=r"output '\.' is a non-empty directory"):
        prepare_output(".")
    with pytest.raises(ValueError, match=r"output '\.' is a non-empty directory"):
        prepare_output(".", overwrite=True)


def test_single_file_checks_and_atomic_write(tmp_path):
    path = tmp_path / "plot.png"
    with atomic_file(path) as tmp:
        assert tmp.parent == tmp_path and tmp.suffix == ".png"
        tmp.write_bytes(b"one")
    assert path.read_bytes() == b"one"
    with pytest.raises(ValueError, match=r"'.*plot.png' exists; pass --overwrite"):
        check_output_file(path)
    with pytest.raises(RuntimeError):
        with atomic_file(path, overwrite=True) as tmp:
            tmp.write_bytes(b"half")
            raise RuntimeError
    assert path.read_bytes() == b"one" and _entries(tmp_path) == ["plot.png"]
    link = tmp_path / "link.png"
    link.symlink_to(path)
    with atomic_file(link, overwrite=True) as tmp:
        tmp.write_bytes(b"two")
    assert link.is_symlink() and path.read_bytes() == b"two"
    with pytest.raises(ValueError, match="does not exist"):
        check_output_file(tmp_path / "missing" / "x.png")
    with pytest.raises(ValueError, match="is a directory"):
        check_output_file(tmp_path)


def _concurrent_run(out, name, barrier, results):
    """One run of two: stage a file, wait until the other has staged too, then commit."""
    try:
        with staged_output(out, "test") as stage:
            (stage / f"{name}.txt").write_text(name)
            (stage / "shared.txt").write_text(name)
            barrier.wait(timeout=30)
        results.put((name, "ok"))
    except ValueError as exc:
        results.put((name, str(exc)))


@pytest.mark.parametrize("stagger", [0.0, 0.3])
def test_two_processes_into_one_new_directory(tmp_path, stagger):
    """Issue 14: two runs into the same new output directory at once; both used to
    succeed, the later replacing the earlier without --overwrite. Now one commits and
    the other refuses in one line naming the directory; nothing is mixed or left over."""
    import multiprocessing
    import time
    ctx = multiprocessing.get_context("fork")
    out = tmp_path / "res"
    barrier, results = ctx.Barrier(2), ctx.Queue()
    procs = []
    for name in ("a", "b"):
        procs.append(ctx.Process(target=_concurrent_run, args=(out, name, barrier, results)))
        procs[-1].start()
        time.sleep(stagger)
    for p in procs:
        p.join(60)
        assert p.exitcode == 0
    got = dict(results.get(timeout=5) for _ in procs)
    winners = [n for n, r in got.items() if r == "ok"]
    assert len(winners) == 1, got
    (loser,) = set(got) - set(winners)
    msg = got[loser]
    assert str(out) in msg and "another pvhosting run" in msg and "\n" not in msg
    w = winners[0]
    assert _entries(out) == [MANIFEST, f"{w}.txt", "shared.txt"]
    assert (out / "shared.txt").read_text() == w
    assert json.loads((out / MANIFEST).read_text())["files"] == [f"{w}.txt", "shared.txt"]


def test_stale_claim_is_taken_over_and_a_live_one_refuses(tmp_path):
    from studies.output import CLAIM
    out = tmp_path / "res"
    out.mkdir()
    (out / CLAIM).write_text("999999999\n")                 # no such process
    _write(out, {"r.md": "x"})
    assert _entries(out) == [MANIFEST, "r.md"]
    (out / CLAIM).write_text(f"{os.getppid()}\n")           # a live process holds it
    with pytest.raises(ValueError, match=r"another pvhosting run \(process \d+\) is writing there"):
        _write(out, {"r.md": "y"}, overwrite=True)
    assert (out / "r.md").read_text() == "x"
    (out / CLAIM).unlink()
