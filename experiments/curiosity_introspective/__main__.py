"""``python -m experiments.curiosity_introspective``: run (or resume) the study."""

from experiments.curiosity_introspective.study import console

if __name__ == "__main__":
    console()
