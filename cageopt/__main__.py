import sys

from cageopt.cli import main

sys.exit(main())
