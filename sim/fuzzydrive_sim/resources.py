"""The files installed with the simulator (``fuzzydrive_sim/data``): robot files and the source
of the simavr harness. Found through `importlib.resources`, from a checkout or a wheel alike.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path


def data_dir() -> Path:
    """The package's data folder (a real folder: the package is installed as files)."""
    return Path(str(resources.files("fuzzydrive_sim").joinpath("data")))


def robot_file(name: str = "default.toml") -> Path:
    """A packaged robot file (default: the paper's robot)."""
    return data_dir() / "robots" / name


def harness_sources() -> list[Path]:
    """The simavr harness's C sources and header (``make harness`` builds them)."""
    return sorted((data_dir() / "harness").glob("fd_simavr.*"))
