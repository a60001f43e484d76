"""Run a module's docstring examples safely."""

import doctest
import gc


def run_doctests(mod) -> doctest.TestResults:
    """``doctest.testmod`` with garbage collection held.

    doctest's pdb reset walks ``linecache`` while garbage collection may drop the entries that
    sympy's ``lambdify`` registered (a KeyError race in CPython 3.11): collect first, then hold.
    """
    gc.collect()
    gc.disable()
    try:
        return doctest.testmod(mod, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    finally:
        gc.enable()
