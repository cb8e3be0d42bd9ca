import sys

from usv_mj.cli import main

sys.exit(main())
