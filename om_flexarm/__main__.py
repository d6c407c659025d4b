"""``python -m om_flexarm ARGS``: the om-flexarm command line."""
import sys

from .cli import main

sys.exit(main())
