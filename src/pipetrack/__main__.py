"""``python -m pipetrack`` runs the command-line interface."""

from pipetrack.cli import main

if __name__ == "__main__":
    main()
