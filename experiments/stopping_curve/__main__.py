from experiments.stopping_curve.run import console

if __name__ == "__main__":
    console()
