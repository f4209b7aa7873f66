"""``python -m experiments.soak`` (``make soak``): both runs, the results file and the table."""

from experiments.soak.run import console

if __name__ == "__main__":
    console()
