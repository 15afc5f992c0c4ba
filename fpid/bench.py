"""`python -m fpid.bench`: the kernels side by side, scenario batches, the pool's speed-up (fpid.app.bench)."""

if __name__ == "__main__":
    from fpid.app.bench import main

    main()
