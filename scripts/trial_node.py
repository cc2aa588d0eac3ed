#!/usr/bin/python3
"""One experiment trial beside a running stack (launch/trial.launch; whereami_tools.trial)."""
from whereami_tools.trial import main

if __name__ == "__main__":
    main()
