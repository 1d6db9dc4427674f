"""Package names that resolve on first use (PEP 562).

A package whose modules pull in heavy libraries (scipy) lists its public names here instead of
importing them, so that ``poolcap --help`` and the light commands do not wait for them.
"""

from __future__ import annotations

import importlib
import sys


def lazy_attributes(package: str, where: dict[str, str]):
    """A module ``__getattr__`` for ``package``: name -> the submodule (relative) that defines it."""

    def __getattr__(name: str):
        if name not in where:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(f".{where[name]}", package), name)
        setattr(sys.modules[package], name, value)  # later look-ups skip this function
        return value

    return __getattr__
