"""The files installed with the package (``fuzzydrive/data``): the paper's rule bases and the
tuned parameter files. Found through `importlib.resources`, from a checkout or a wheel alike.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path


def data_dir() -> Path:
    """The package's data folder (a real folder: the package is installed as files)."""
    return Path(str(resources.files("fuzzydrive").joinpath("data")))


def rules_file(name: str) -> Path:
    """A packaged rule base, e.g. ``rules_file("paper_gains.fis")``."""
    return data_dir() / "rules" / name


def params_dir() -> Path:
    """The packaged tuned parameter files, ``tuned_<controller>.toml`` (`fuzzydrive tune`)."""
    return data_dir() / "params"
