"""fuzzydrive: a hybrid Fuzzy-PID controller for differential-drive robots, and its tools."""

__version__ = "0.1.0"
