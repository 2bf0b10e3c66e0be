"""Make the independent reference models (``feeder_reference``) importable from
these tests whatever pytest's import mode (``prepend`` adds this directory to
``sys.path`` by itself, ``importlib`` does not)."""

import sys
from pathlib import Path

_HERE = str(Path(__file__).resolve().parent)
if _HERE not in sys.path:
    sys.path.insert(0, _HERE)
