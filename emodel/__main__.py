import sys

from emodel.cli import main

sys.exit(main())
