"""ncl_sumo: game-theoretic cooperative driving of CAVs in mixed traffic, on Eclipse SUMO."""

__version__ = "0.1.0"
