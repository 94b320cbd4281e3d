"""`python -m fuzzydrive`: the same CLI as the `fuzzydrive` console script."""

from fuzzydrive.cli import entry

entry()
