# Slurm through submitit (hydra-submitit-launcher): every job is a Slurm job of one task on one core.
#   keepaway-bench train -m +study=vision hydra/launcher=slurm hydra.launcher.partition=<partition>
# The sweep folder must be on storage the nodes share; submitit's own logs go to .submitit/ beside it.
defaults:
  - submitit_slurm

timeout_min: 240     # a 40-hour Sarsa trial takes about a minute, a DQN trial tens of minutes
cpus_per_task: 1
tasks_per_node: 1
mem_gb: 4
nodes: 1
submitit_folder: ${hydra.sweep.dir}/.submitit/%j
