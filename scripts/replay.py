#!/usr/bin/python3
"""scripts/whereami replay: a recorded bag played into our localisers and scored
(whereami_tools.replay; docs/replay.md)."""
import sys

from whereami_tools.replay import main

if __name__ == "__main__":
    sys.exit(main())
