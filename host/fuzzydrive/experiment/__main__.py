"""``python -m fuzzydrive.experiment experiment|tune ...`` (same as ``fuzzydrive experiment``)."""

import sys

from fuzzydrive.experiment.cli import main

sys.exit(main())
