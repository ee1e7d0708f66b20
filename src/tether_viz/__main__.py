from tether_viz.cli import main
import sys

sys.exit(main())
