"""`fuzzydrive ui`: a ground station in the browser (live plots, control, parameters, logs).

``fuzzydrive.ui.bridge`` owns the robot link (one thread), ``fuzzydrive.ui.server`` serves the
page and its WebSocket (aiohttp), ``fuzzydrive.ui.fields`` is the table of which telemetry
fields are plotted where, ``fuzzydrive.ui.cli`` is the subcommand. See docs/ground-station.md.
"""

from __future__ import annotations
