"""`python -m fpid.run +experiment=paper`: tune, compare and write one run (the Hydra app, fpid.app.main)."""

if __name__ == "__main__":
    from fpid.app.main import entry

    entry()
