hydra:
  run:
    dir: outputs/${now:%Y-%m-%d}/${now:%H-%M-%S}
  sweep:
    dir: results/v1/study/learners_tuned
    subdir: ${hydra.job.num}
  launcher:
    _target_: hydra_plugins.hydra_joblib_launcher.joblib_launcher.JoblibLauncher
    n_jobs: 2
    backend: loky
    prefer: processes
    require: null
    verbose: 0
    timeout: null
    pre_dispatch: 2*n_jobs
    batch_size: auto
    temp_folder: null
    max_nbytes: null
    mmap_mode: r
  sweeper:
    _target_: hydra._internal.core_plugins.basic_sweeper.BasicSweeper
    max_batch_size: null
    params:
      algorithm: dqn,dqn_tuned,ppo,ppo_tuned
      seed: range(5)
  help:
    app_name: ${hydra.job.name}
    header: '${hydra.help.app_name} is powered by Hydra.

      '
    footer: 'Powered by Hydra (https://hydra.cc)

      Use --hydra-help to view Hydra specific help

      '
    template: '${hydra.help.header}

      == Configuration groups ==

      Compose your configuration from those groups (group=option)


      $APP_CONFIG_GROUPS


      == Config ==

      Override anything in the config (foo.bar=value)


      $CONFIG


      ${hydra.help.footer}

      '
  hydra_help:
    template: 'Hydra (${hydra.runtime.version})

      See https://hydra.cc for more info.


      == Flags ==

      $FLAGS_HELP


      == Configuration groups ==

      Compose your configuration from those groups (For example, append hydra/job_logging=disabled
      to command line)


      $HYDRA_CONFIG_GROUPS


      Use ''--cfg hydra'' to Show the Hydra config.

      '
    hydra_help: ???
  hydra_logging:
    version: 1
    root: null
    disable_existing_loggers: false
  job_logging:
    version: 1
    root: null
    disable_existing_loggers: false
  env: {}
  mode: MULTIRUN
  searchpath: []
  callbacks: {}
  output_subdir: null
  overrides:
    hydra:
    - hydra.output_subdir=null
    - hydra/job_logging=none
    - hydra/hydra_logging=none
    - hydra.sweep.dir=results/v1/study/learners_tuned
    - hydra.launcher.n_jobs=2
    - hydra.mode=MULTIRUN
    task:
    - +study=learners_tuned
    - progress=false
  job:
    name: sweep
    chdir: null
    override_dirname: +study=learners_tuned,progress=false
    id: ???
    num: ???
    config_name: train
    env_set: {}
    env_copy: []
    config:
      override_dirname:
        kv_sep: '='
        item_sep: ','
        exclude_keys: []
  runtime:
    version: 1.3.8
    version_base: '1.3'
    cwd: /work/main
    config_sources:
    - path: hydra.conf
      schema: pkg
      provider: hydra
    - path: keepaway_bench.configs
      schema: pkg
      provider: main
    - path: ''
      schema: structured
      provider: schema
    output_dir: ???
    choices:
      study: learners_tuned
      algorithm: sarsa
      task: 3v2
      hydra/env: default
      hydra/callbacks: null
      hydra/job_logging: none
      hydra/hydra_logging: none
      hydra/hydra_help: default
      hydra/help: default
      hydra/sweeper: basic
      hydra/launcher: local
      hydra/output: default
  verbose: false
task:
  keepers: 3
  takers: 2
  length: 20.0
  width: 20.0
  profile: modern
  perception: full
  turnover_cycles: 4
  possession_radius: 1.085
  max_episode_cycles: 0
  soccer_artifacts: true
  controlled_ball_stops: null
  communication: true
  see_phase: random
  version: 1
  physics: rcss
  contact_elasticity: null
  contact_friction: null
algorithm:
  name: sarsa
  alpha: 0.125
  gamma: 1.0
  lam: 0.0
  epsilon: 0.01
  trace_cutoff: 0.01
  max_traces: 100000
  memory: 1048576
  tilings: 32
  tile_widths: keepaway06
  learning: true
  state_vars: all
  random_range: null
budget:
  sim_hours: 40.0
  episodes: null
agents: null
teammates: null
init_from: null
seed: 0
out: null
progress: false
checkpoint_every_sim_hours: 5.0
resume: null
fused: null
eval_every_sim_hours: 40.0
eval_episodes: 1000
eval_fields: null
logger: none
