"""pvhosting models: inverter Norton equivalents, the grid, delay models,
frequency sweeps into xarray Datasets, scans, networks and netCDF archives.

The names a user reaches for first are here; everything else lives in its
submodule. From the bottom of the stack up (a module imports only what lies
below it):

* parameters: ``impedance.errors``, ``impedance.checks`` (accepted ranges and
  number checks), ``impedance.pll`` (PLL, dc link, feed-forward),
  ``impedance.gfm`` (grid-forming control), ``impedance.parameters``
  (``Inverter``, ``Grid``, plant files);
* models: ``impedance.delay``, ``impedance.norton_model`` (eqs. 1, 6-9),
  ``impedance.statespace``, ``impedance.sampled``, ``impedance.powerflow``;
* ports: ``impedance.ports`` (the protocol criteria consume),
  ``impedance.gfm_model`` (the grid-forming unit as a dq port),
  ``impedance.dq_model`` (the inverter with its PLL as a dq port),
  ``impedance.network``, ``impedance.scan``;
* data: ``impedance.dataset``, ``impedance.sweeps``, ``impedance.archive``,
  ``impedance.scanfile``;
* the time domain: ``impedance.timedomain`` (four simulators).
"""

from .archive import open_archive, write_archive
from .dataset import toolkit_version
from .norton_model import norton
from .network import Network
from .parameters import Grid, Inverter, load_plant
from .dq_model import dq_admittance
from .pll import PLL, DCLink
from .ports import as_port
from .scan import Scan, to_frd
from .scanfile import read_scan, write_scan
from .sweeps import sweep

# loaded so that the submodules are attributes of the package
from . import dq_model, powerflow, sampled, statespace, timedomain  # noqa: F401

__version__ = toolkit_version()

__all__ = ["Inverter", "Grid", "Network", "Scan", "PLL", "DCLink", "load_plant", "norton", "sweep",
           "dq_admittance", "read_scan", "write_scan", "write_archive", "open_archive", "as_port",
           "to_frd"]
