"""``python -m experiments.curiosity``: run (or resume) the study, write data/curiosity/."""

from experiments.curiosity.run import console

if __name__ == "__main__":
    console()
