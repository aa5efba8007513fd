"""``python -m navlab`` runs the command line."""

from navlab.cli import main

if __name__ == "__main__":
    main()
