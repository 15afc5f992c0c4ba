# fpid: compose plant, controller, simulation, fitness, search bounds and optimizer; add an experiment with +experiment=NAME.
defaults:
  - plant: auv_depth
  - controller: fuzzy_pid
  - sim: step
  - fitness: paper
  - bounds: paper
  - optimizer: pso
  - _self_

experiment_name: default
seed: 0          # every random choice (swarm, sensor noise) flows from this
workers: 2       # processes evaluating the swarm
resume: false    # continue from checkpoint.* in hydra.run.dir
debug: false     # show tracebacks for configuration errors
progress: true   # progress bar over the optimizer's evaluations
figures: true    # figures/*.png (false for large sweeps)
traces: true     # traces.mcap (false for large sweeps)
memory_limit_gb: null  # refuse a run whose signals and traces would need more (null: half this machine's RAM)

hydra:
  run:
    dir: runs/${experiment_name}/${now:%Y-%m-%d_%H-%M-%S}
  sweep:
    dir: runs/multirun/${experiment_name}/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}
  job:
    chdir: false
  callbacks:
    validate_sweep:  # every job of a sweep is validated before the first one runs
      _target_: fpid.sweep_check.ValidateSweep
