"""``python -m perftime.blender build -o dist/``: build the Blender extension zip."""

import sys

from perftime.blender.build import main

sys.exit(main())
