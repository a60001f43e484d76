"""Test-session settings.

``backend="auto"`` (the default of ``compile``) means Python unless ``LGRAPH_BACKEND`` says
otherwise; the suite pins it to the Python right-hand side so that it behaves the same in any
environment (``LGRAPH_BACKEND=numba python -m pytest`` runs everything compiled). Tests of
the numba backend ask for it by name.
"""

import os

os.environ.setdefault("LGRAPH_BACKEND", "python")
