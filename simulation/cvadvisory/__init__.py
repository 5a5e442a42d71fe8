"""Cloud-in-the-loop SUMO testbed: local cloud, simulation driver, experiments and reports."""

__version__ = "0.1.0"
