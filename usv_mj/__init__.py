"""usv-mj: a MuJoCo physics-fidelity toolkit for unmanned surface vehicles."""

__version__ = "0.1.0"
