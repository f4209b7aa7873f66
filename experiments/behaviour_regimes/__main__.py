from experiments.behaviour_regimes.study import console

if __name__ == "__main__":
    console()
