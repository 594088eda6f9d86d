"""``python -m pipeline``: the headforge command line."""

from pipeline.cli import main

main()
