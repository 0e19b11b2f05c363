"""``python -m ductile`` runs the command line."""

import sys

try:
    from .cli import main
except KeyboardInterrupt:  # Ctrl-C while the command line is being imported
    sys.stderr.write("ductile: interrupted\n")
    sys.exit(130)

sys.exit(main())
