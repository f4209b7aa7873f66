from experiments.fig1_full_speed.run import console

if __name__ == "__main__":
    console()
