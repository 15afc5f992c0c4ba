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
resume: false    # continue from checkpoint.* in hydra.run.dir (or every unfinished job of hydra.sweep.dir)
overwrite: false # replace a hydra.run.dir / hydra.sweep.dir that holds results (refused otherwise)
debug: false     # show tracebacks for configuration errors
progress: true   # progress bar over the optimizer's evaluations
figures: true    # figures/*.png (false for large sweeps)
traces: true     # traces.mcap (false for large sweeps)
memory_limit_gb: null  # refuse a run whose signals and traces would need more (null: half this machine's RAM)
given:           # with optimizer.budget=0: evaluate this controller as the tuned row (unset parameters: the baseline's)
  kp0: null
  ki0: null
  kd0: null
  ke: null
  kec: null
  ku: null
  source: null   # where it came from (analysis.pareto --pick writes the run's pareto.parquet)
  recorded: null # its metrics there (ITAE, Ts, OS, Eu, Sr, TV, J): the console shows this run against them

hydra:
  run:
    dir: runs/${experiment_name}/${now:%Y-%m-%d_%H-%M-%S}
  sweep:
    dir: runs/multirun/${experiment_name}/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}
  job:
    name: run  # the app's name (hence run.log), wherever its module lives
    chdir: false
  help:
    app_name: fpid
    template: |-
      python -m fpid.run: tune a fuzzy PID depth controller (Ding & Jia) and compare it with the paper.

      Examples
        python -m fpid.run +experiment=paper                      the paper's run (make paper)
        python -m fpid.run +experiment=paper optimizer=cmaes seed=3
        python -m fpid.run +experiment=pareto                     a Pareto front (NSGA-II)
        python -m fpid.run +experiment=robust                     tuned over 25 plant and step conditions
        python -m fpid.run -m +experiment=paper 'seed=range(0,10)' figures=false traces=false
        python -m fpid.run +experiment=paper hydra.run.dir=RUN resume=true   continue an interrupted run

      Groups (pick with GROUP=NAME)
      $APP_CONFIG_GROUPS
      Main keys
        seed, workers, resume, overwrite, debug, progress, figures, traces, memory_limit_gb
        sim.{dt, duration, step, step_time, staircase, disturbance.*}
        controller.{kp0, ki0, kd0, ke, kec, ku, output_scales.*, u_max, derivative_filter, derivative_kick,
                    command_rate, prefilter, anti_windup, tracking_time}
        fitness.{weights.*, overshoot_tolerance, energy_tolerance, saturation_tolerance, penalty,
                 scenarios, aggregate, cvar_alpha}
        bounds.{kp0, ki0, kd0, ke, kec, ku}    optimizer.{budget, constraints, ...}    plant.deviation.*

      Analysis: python -m analysis.{calibrate, aggregate, robustness, optimizers, pareto, runs, open_choices,
                readme_tables} --help
      The composed config (--cfg job to print it):
      $CONFIG
  sweeper:  # Hydra's basic sweeper, composing one job per distinct group choice before launching, not every job
    _target_: hydra_plugins.fpid_sweeper.fpid_sweeper.FpidSweeper
  callbacks:
    validate_sweep:  # every job of a sweep is validated before the first one runs
      _target_: fpid.app.sweep_check.ValidateSweep
