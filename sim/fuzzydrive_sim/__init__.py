"""fuzzydrive_sim: the simulators — the host-built core against a plant model, and the real
firmware ELF in simavr (:mod:`fuzzydrive_sim.simavr`)."""

from fuzzydrive_sim.urls import register

__all__ = ["register"]
