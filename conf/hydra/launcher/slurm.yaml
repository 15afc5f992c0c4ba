# SLURM preset: hydra/launcher=slurm. Edit partition/account/time for your cluster.
defaults:
  - submitit_slurm

partition: null        # e.g. compute
account: null
timeout_min: 30        # a paper run takes seconds; sweeps of many jobs need no more per job
cpus_per_task: 2       # matches workers=2
mem_gb: 4
tasks_per_node: 1
nodes: 1
array_parallelism: 64  # jobs of one sweep running at once
setup: []              # shell lines before each job, e.g. ["source ~/fpid/.venv/bin/activate"]
