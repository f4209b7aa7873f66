"""``python -m experiments.soak`` (``make soak``): both runs, the results file and the table."""

from experiments.common.cli import cli
from experiments.soak.run import main
from experiments.soak.settings import SoakSettings

if __name__ == "__main__":
    main(cli(SoakSettings, "experiments.soak"))
