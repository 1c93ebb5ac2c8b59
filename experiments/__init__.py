"""The experiments' YAML files, installed with the package as ``lmcb.experiments``.

How an experiments file is found, in one place: ``path(name)``. The folder ``experiments/`` of
the checkout is the package ``lmcb.experiments`` (pyproject.toml's package-dir), and its YAML
files are the package's data (package-data ``*.yaml``, ``scenes/*.yaml``), read with
``importlib.resources``. In a checkout (an editable install) ``path`` gives the checkout's own
files; after ``pip install .`` anywhere, the copies installed beside the code, so that
``lmcb cases`` and ``lmcb case ID`` work outside a checkout.

The code below the command line never looks a file up: the grid, the figures, the claims, the
stability suite, the accuracy-cost study and the verification scenes are arguments of the
functions that read them, and only the defaults of ``lmcb``'s options come from here
(tests/test_layers.py checks that nothing else imports this package). A file referred to from
inside an experiments file (a grid's ``base_scene``, a stability case's ``base``, a study
problem's ``scene``) is relative to the file that names it.

    >>> from lmcb.experiments import path
    >>> path("grid.yaml"), path("scenes/sod.yaml")
"""
from importlib import resources
from pathlib import Path


def path(name: str) -> Path:
    """The installed experiments file ``name`` (e.g. ``grid.yaml``, ``scenes/sod.yaml``).

    pip installs a package as a directory, never zipped, so the resource is a file on disk.
    """
    return Path(str(resources.files(__name__).joinpath(name)))
