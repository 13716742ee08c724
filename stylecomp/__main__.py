import sys

from stylecomp.cli import main

sys.exit(main())
