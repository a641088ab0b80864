import sys

from auv_mj.cli import main

sys.exit(main())
