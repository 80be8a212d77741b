"""`python -m mjx_atron` is the mjx-atron command."""

import sys

from mjx_atron.cli import main

sys.exit(main())
