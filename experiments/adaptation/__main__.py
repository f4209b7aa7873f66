"""``python -m experiments.adaptation``: select α, run the study, write data/adaptation/."""

from experiments.adaptation.run import main
from experiments.adaptation.settings import AdaptationSettings
from experiments.common.cli import cli

if __name__ == "__main__":
    main(cli(AdaptationSettings, "experiments.adaptation"))
