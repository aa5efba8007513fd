"""``python -m navlab`` runs the command line."""

from navlab.cli import main

main()
