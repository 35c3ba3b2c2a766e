import sys

from splatwear.cli import main

sys.exit(main())
