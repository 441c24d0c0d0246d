"""windmill_fe: nonlinear structural dynamics of rotating machinery (rotor/stator rub)."""
from windmill_fe.errors import ConvergenceError, ModelError, Problem
from windmill_fe.model import Material, Model, Node, Spool
from windmill_fe.system.assembly import LinearSystem, assemble
from windmill_fe.version import __version__


def load_model(path_or_text=None, overrides=None, *, text=None):
    """Load a YAML model: a path, a shipped model name or YAML text (see
    :func:`windmill_fe.io.load_model`)."""
    from windmill_fe.io import load_model as _load
    return _load(path_or_text, overrides=overrides, text=text)


__all__ = ["ConvergenceError", "ModelError", "Problem", "Material", "Model", "Node", "Spool",
           "LinearSystem", "assemble", "load_model"]
