"""The cli wing: the ``lgraph`` command line.

:mod:`lgraph.cli.main` parses the command line and runs the commands (``equations``,
``linearize``, ``simulate``, ``draw``, ``systems``, ``components``, ``example``,
``reproduce``); :mod:`lgraph.cli.sweep` is ``lgraph sweep``, :mod:`lgraph.cli.reproduce`
``lgraph reproduce``; :mod:`lgraph.cli.target` opens a netlist or a prebuilt system with
``--set`` values; :mod:`lgraph.cli.text` formats tables; :mod:`lgraph.cli.common` holds what the
commands share. Every command imports the wings it needs inside the command, so
``lgraph --version`` loads none of them.

Layer: the top wing, below only the package face (``docs/architecture.md``, "Layers").

Examples
--------
>>> from lgraph.cli import main
>>> try:
...     main(["--version"])
... except SystemExit as exc:
...     print("exit", exc.code)
lgraph 0.1.0
exit 0
"""

from lgraph.cli.main import main

__all__ = ["main"]
