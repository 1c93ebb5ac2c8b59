"""The YAML loader of scenes, grids and figure specs: a module of its own, so that a process that
only reads YAML (a figure, a table) does not import the engine and numba with ``lmcb.engine.scene``."""
import re

import yaml


class SceneLoader(yaml.SafeLoader):
    """YAML 1.1's float rule needs a signed exponent (``1e+11``); scenes may write ``1e11``."""


SceneLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
                  |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
                  |\.[0-9_]+(?:[eE][-+]?[0-9]+)?
                  |[-+]?\.(?:inf|Inf|INF)
                  |\.(?:nan|NaN|NAN))$""", re.X),
    list("-+0123456789."))


def load_yaml(text: str):
    """Parse scene YAML (safe loader, with exponent floats such as 1e11 read as numbers)."""
    return yaml.load(text, Loader=SceneLoader)
