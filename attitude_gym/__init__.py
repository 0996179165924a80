"""AttitudeGym: the one import package of the ``attitude-gym`` distribution.

Subpackages: :mod:`attitude_gym.envs` (the Gymnasium envs; importing it registers the
``AttitudeGym/...`` ids), :mod:`attitude_gym.guidance` (Basilisk's attitude guidance),
:mod:`attitude_gym.agents` (controllers and the run machinery) and the command line
:mod:`attitude_gym.train` (``attitude-gym-train``, or ``python train.py`` in a checkout).
``import attitude_gym`` itself loads none of them (no numba, no torch).

Why one package: the distribution used to install the top-level names ``envs``, ``agents``,
``guidance`` and ``train``, which PyPI's ``envs``, ``agents``/``openai-agents`` and Microsoft's
``guidance`` install too; one shadowed the other, and uninstalling one deleted the other's files.
Docstrings and the README still write ``envs.core``, ``agents.runs.run`` ...: those are the
subpackages of this package (``from attitude_gym import envs``), never the top-level names.

Why symlinks: the repository keeps its layout (``envs/``, ``guidance/``, ``agents/`` and
``train.py`` at the top); ``attitude_gym/envs``, ``guidance``, ``agents`` and ``train.py`` are
relative links to them. A checkout (or ``PYTHONPATH=$PWD``), an editable install, pytest and mypy
therefore see plain directories, with no import hook and no module loaded under two names;
setuptools copies through the links, so a wheel or sdist holds real files under ``attitude_gym/``.
Windows: a source checkout needs git's symlinks (``git config core.symlinks true``, which needs
Developer Mode or admin rights), else the links are text files and ``attitude_gym.envs`` does not
import; ``pip install`` from a wheel or sdist is unaffected.
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("attitude-gym")
except PackageNotFoundError:  # a source checkout on PYTHONPATH, not installed
    __version__ = "0.0.0+unknown"

__all__ = ["__version__"]
