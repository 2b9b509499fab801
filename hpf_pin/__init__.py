"""hpf_pin: observer-based hybrid position/force control of URDF arms, on Pinocchio.

The public API: load a config, build the closed loop, run it, measure it.

    >>> from hpf_pin import load_config, build_scenario, compute_metrics
    >>> result = build_scenario(load_config("configs/paper_two_link.yaml")).run()
    >>> compute_metrics(result)["rms_force_error"]  # [N]
"""

from .config import ScenarioConfig, load_config, parse_config, preset_path
from .controllers import Controller, Reference
from .environment import ContactEnvironment
from .errors import ConfigError, DivergenceError, FrameNotFound, HpfPinError, ModelError
from .init import InitResult, scenario_for, write_config
from .methods import CONTROLLERS, OBSERVERS
from .metrics import compute_metrics
from .observers import Observer
from .plant import Plant
from .rbf import RBFNetwork
from .robot import ModelTerms, RobotModel
from .runfolder import SavedRun, read_run, write_run
from .scenario import build_scenario
from .simulation import Simulation, SimulationResult

__version__ = "0.1.0"

__all__ = [
    "CONTROLLERS",
    "OBSERVERS",
    "ConfigError",
    "ContactEnvironment",
    "Controller",
    "DivergenceError",
    "FrameNotFound",
    "HpfPinError",
    "InitResult",
    "ModelError",
    "ModelTerms",
    "Observer",
    "Plant",
    "RBFNetwork",
    "Reference",
    "RobotModel",
    "SavedRun",
    "ScenarioConfig",
    "Simulation",
    "SimulationResult",
    "build_scenario",
    "compute_metrics",
    "load_config",
    "parse_config",
    "preset_path",
    "read_run",
    "scenario_for",
    "write_config",
    "write_run",
]
