#!/usr/bin/python3
"""The soak's watch node beside a running stack (launch/soak.launch; whereami_tools.soak_watch)."""
from whereami_tools.soak_watch import main

if __name__ == "__main__":
    main()
