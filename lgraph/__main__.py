import sys

from lgraph.cli.main import main

sys.exit(main())
