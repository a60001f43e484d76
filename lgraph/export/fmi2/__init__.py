"""Package data of FMI 2.0 export: the standard's headers (with their BSD licence,
``LICENSE.txt``), the FMI 2 function set over lgraph's generated C (``lgraph_fmu2.c``) and
the co-simulation solver (``lgraph_ros2.c``); :mod:`lgraph.export.fmu` copies them into an
FMU's ``sources/``."""
