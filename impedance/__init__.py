"""pvhosting models: inverter Norton equivalents, the grid, delay models,
frequency sweeps into xarray Datasets, and netCDF archives."""

from .archive import open_archive, write_archive
from .dataset import make_dataset, toolkit_version, validate_dataset
from .delay import DELAY_MODELS, check_delay_model, delay_response, pade_coefficients, pade_order
from .inverter import (Norton, characteristic, characteristic_parts, current_gain, grid_impedance, norton,
                       norton_admittance, norton_gain, output_admittance, pr_controller)
from .parameters import Grid, Inverter, load_plant, transformer_inductance
from .sampled import (DISCRETIZATIONS, SampledModel, alone_model, delay_split, plant_matrices,
                      pr_discrete, sampled_admittance, sampled_model, sampling_period,
                      transition_family)
from .simulation import growth_rate, rated_current, simulate
from .statespace import (CountFamily, StateSpace, count_family, inverter_statespace,
                         pade_realization, population_statespace, rational_delay_order)
from .sweep import check_frequency, frequency_grid, inverters_from_sweep, sweep

__version__ = toolkit_version()

__all__ = ["Inverter", "Grid", "load_plant", "transformer_inductance", "DELAY_MODELS",
           "check_delay_model", "delay_response", "pade_coefficients", "pade_order", "Norton",
           "norton", "current_gain", "output_admittance", "norton_admittance", "norton_gain",
           "grid_impedance", "pr_controller", "characteristic", "characteristic_parts", "frequency_grid",
           "check_frequency", "sweep", "inverters_from_sweep", "make_dataset",
           "validate_dataset", "toolkit_version", "write_archive", "open_archive",
           "CountFamily", "StateSpace", "count_family", "inverter_statespace", "pade_realization",
           "population_statespace", "rational_delay_order", "DISCRETIZATIONS", "SampledModel",
           "alone_model", "delay_split", "plant_matrices", "pr_discrete", "sampled_admittance",
           "sampled_model", "sampling_period", "transition_family", "growth_rate", "rated_current",
           "simulate"]

# issue 9: ports, scans, networks
from .network import Network
from .ports import Port, as_port
from .scan import Scan, to_frd
from .scanfile import read_scan, write_scan

__all__ += ["Port", "as_port", "Scan", "to_frd", "read_scan", "write_scan", "Network"]

# issue 11: PLL, operating point, dq model
from .dq_model import PLLPort, dq_admittance, dq_port, dq_population_poles, pll_statespace
from .operating_point import ClassPoint, OperatingPoint, operating_point
from .pll import PLL, DCLink

__all__ += ["PLL", "DCLink", "operating_point", "OperatingPoint", "ClassPoint", "dq_admittance",
            "dq_port", "PLLPort", "pll_statespace", "dq_population_poles"]
