"""MATLAB-compatible fuzzy inference: membership functions, .fis files and the engine."""

from fuzzydrive.fuzzy.engine import DEFAULT_POINTS, Engine, defuzzify, evalfis
from fuzzydrive.fuzzy.fisfile import FisFormatError, format_fis, parse_fis, read_fis, write_fis
from fuzzydrive.fuzzy.membership import MF_KINDS, evaluate_mf
from fuzzydrive.fuzzy.model import FIS, FisError, MembershipFunction, Rule, Variable

__all__ = [
    "DEFAULT_POINTS",
    "FIS",
    "MF_KINDS",
    "Engine",
    "FisError",
    "FisFormatError",
    "MembershipFunction",
    "Rule",
    "Variable",
    "defuzzify",
    "evalfis",
    "evaluate_mf",
    "format_fis",
    "parse_fis",
    "read_fis",
    "write_fis",
]
