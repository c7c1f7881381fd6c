# Local parallel jobs with Hydra's joblib launcher (hydra-joblib-launcher): one process per job, all cores.
defaults:
  - joblib
n_jobs: -1        # all cores; e.g. hydra.launcher.n_jobs=2
backend: loky     # separate processes (the simulator and learners are not thread-safe to share)
