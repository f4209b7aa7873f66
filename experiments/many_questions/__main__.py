"""``python -m experiments.many_questions`` (draw the figure with ``.plot``)."""

from experiments.many_questions.run import console

if __name__ == "__main__":
    console()
