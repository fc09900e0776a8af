"""pytest's importlib mode registers this folder's parent as a namespace package "exo_hw_can" that hides the real
one (the root conftest.py puts the sources on sys.path): drop the stand-in and import the real package before the
tests are collected."""

import importlib
import sys

if getattr(sys.modules.get("exo_hw_can"), "__file__", None) is None:
    sys.modules.pop("exo_hw_can", None)
    importlib.import_module("exo_hw_can")
