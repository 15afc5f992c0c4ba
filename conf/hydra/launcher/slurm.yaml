# SLURM preset: hydra/launcher=slurm. Edit partition/account/time for your cluster.
# fpid_slurm is submitit_slurm with a parent that Ctrl-C / SIGTERM stop at once (scancel of the unfinished
# jobs, the resume line, exit 130) and that names a job lost to scancel or a timeout in one line.
defaults:
  - fpid_slurm

partition: null        # e.g. compute
account: null
timeout_min: 30        # a paper run takes seconds; sweeps of many jobs need no more per job
cpus_per_task: 2       # matches workers=2
mem_gb: 4
tasks_per_node: 1
nodes: 1
array_parallelism: 64  # jobs of one sweep running at once
setup: []              # shell lines before each job, e.g. ["source ~/fpid/.venv/bin/activate"]
poll_s: 15             # sacct at least this often while the parent waits (submitit alone: up to 600 s)
cancel_on_interrupt: true  # Ctrl-C / SIGTERM of the waiting parent scancels the sweep's unfinished jobs
