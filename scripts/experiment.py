#!/usr/bin/python3
"""scripts/whereami experiment: seeded trials of the whole stack and their report
(whereami_tools.experiment; docs/experiment.md)."""
import sys

from whereami_tools.experiment import main

if __name__ == "__main__":
    sys.exit(main())
