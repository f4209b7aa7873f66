from experiments.aliasing.run import console

if __name__ == "__main__":
    console()
