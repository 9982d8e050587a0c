import sys

from demoplan.cli import main

sys.exit(main())
