"""windmill_fe: nonlinear structural dynamics of rotating machinery (rotor/stator rub)."""
from .errors import ConvergenceError, ModelError, Problem
from .model import Material, Model, Node, Spool
from .assembly import LinearSystem, assemble

__version__ = "0.1.0"


def load_model(path, overrides=None):
    """Load a YAML model (see :func:`windmill_fe.io.load_model`)."""
    from .io import load_model as _load
    return _load(path, overrides=overrides)


__all__ = ["ConvergenceError", "ModelError", "Problem", "Material", "Model", "Node", "Spool",
           "LinearSystem", "assemble", "load_model"]
