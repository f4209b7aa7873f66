"""``python -m experiments.soak`` (``make soak``): both runs, the results file and the table."""

import tyro

from experiments.soak.run import main
from experiments.soak.settings import SoakSettings

if __name__ == "__main__":
    main(tyro.cli(SoakSettings))
