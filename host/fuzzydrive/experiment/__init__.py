"""The paper's comparison (Table 6), fairly tuned, with statistics (docs/experiments.md).

Modules: `metrics` (scores any telemetry log), `stats` (mean ± std, paired differences),
`scenarios` (the paper's paths and start offset), `runner` (one run; many through a pluggable
`concurrent.futures` executor), `tune` (fair baselines), `report` (tables, Markdown, figures),
`core` (plan and run), `cli` (`fuzzydrive experiment`, `fuzzydrive tune`), `demo` (`make demo`).
"""
