"""`python -m neurojax`: the same command line as `neurojax`."""
import sys

from neurojax.cli import main

sys.exit(main())
