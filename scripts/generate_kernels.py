#!/usr/bin/env python3
"""Regenerate flexarm_model/kernels/element_kernels.py from the element classes.

The same as ``python -m flexarm_model.codegen [--check]``, but without importing the
package's __init__ (and so the kernels, numba and the generated module itself): it works
while the generated module is stale or broken. Needs sympy and numpy (requirements-dev.txt).
"""
import importlib
import os
import sys
import types

root = os.path.join(os.path.dirname(os.path.abspath(__file__)), os.pardir, "src", "flexarm_model",
                    "flexarm_model")
pkg = types.ModuleType("flexarm_model")
pkg.__path__ = [os.path.normpath(root)]
sys.modules["flexarm_model"] = pkg
sys.exit(importlib.import_module("flexarm_model.codegen").main())
