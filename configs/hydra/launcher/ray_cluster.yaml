# A Ray cluster (hydra-ray-launcher): every job is a Ray task on the cluster this machine is connected
# to. Start or join one with `ray start --head` / `ray start --address=<head>:6379`, or name it:
#   keepaway-bench train -m +study=vision hydra/launcher=ray_cluster hydra.launcher.ray.init.address=<head>:6379
# Every node needs keepaway-bench installed (the same version) and writes into the sweep folder, so the
# folder must be on storage all nodes share (hydra.sweep.dir=/shared/...).
defaults:
  - ray

ray:
  init:
    address: auto    # the running cluster; a ray:// URL or host:port also work
    object_store_memory: null  # the cluster's own (the launcher's 75 MB default is refused when joining a cluster)
  remote:
    num_cpus: 1      # one core per job (the simulator and the learners run on one core)
