"""``attitude_gym.basilisk`` without Basilisk: the import fails with the install command (Basilisk hidden from the import)."""

import importlib
import sys

import pytest


def test_import_without_basilisk_says_how_to_install(monkeypatch):
    for name in [m for m in sys.modules if m == "Basilisk" or m.startswith(("Basilisk.", "attitude_gym.basilisk"))]:
        monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, "Basilisk", None)  # a None entry makes every `import Basilisk...` an ImportError
    with pytest.raises(ImportError, match=r'pip install "attitude-gym\[bsk\]"'):
        importlib.import_module("attitude_gym.basilisk")
