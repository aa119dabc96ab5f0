import sys

from shuntcircuit.cli import main

sys.exit(main())
