import sys

from ncl_sumo.cli import main

sys.exit(main())
