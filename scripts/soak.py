#!/usr/bin/python3
"""scripts/whereami soak: the stack driving to random goals for hours, judged on crashes,
hangs, memory growth and accuracy (whereami_tools.soak; docs/soak.md)."""
import sys

from whereami_tools.soak import main

if __name__ == "__main__":
    sys.exit(main())
