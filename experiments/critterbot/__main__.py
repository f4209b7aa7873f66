"""``python -m experiments.critterbot``: replay the real Critterbot log (``--help``)."""

from experiments.critterbot.run import console

if __name__ == "__main__":
    console()
