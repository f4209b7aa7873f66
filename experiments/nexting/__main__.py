"""``python -m experiments.nexting``: the nexting horde on the Critterbot log (``--help``)."""

from experiments.nexting.run import console

if __name__ == "__main__":
    console()
