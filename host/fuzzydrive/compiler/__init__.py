"""The rule compiler: a fuzzy rule base turned into the firmware's fixed-point lookup table."""

from fuzzydrive.compiler.fixedpoint import POS_ONE, lookup, lookup_batch, position
from fuzzydrive.compiler.header import render_header
from fuzzydrive.compiler.table import (
    DEFAULT_EVAL_GRID,
    DEFAULT_FORMAT,
    DEFAULT_GRID,
    FORMATS,
    CompiledTable,
    CompileError,
    OutputError,
    compile_table,
    measure_error,
)

__all__ = [
    "DEFAULT_EVAL_GRID",
    "DEFAULT_FORMAT",
    "DEFAULT_GRID",
    "FORMATS",
    "POS_ONE",
    "CompileError",
    "CompiledTable",
    "OutputError",
    "compile_table",
    "lookup",
    "lookup_batch",
    "measure_error",
    "position",
    "render_header",
]
