from experiments.fig1.run import console

if __name__ == "__main__":
    console()
