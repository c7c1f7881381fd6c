hydra:
  run:
    dir: outputs/${now:%Y-%m-%d}/${now:%H-%M-%S}
  sweep:
    dir: results/v1/study/physics_transfer/benchmarks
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
      algorithm: random,always_hold,handcoded
      task.perception: full,unrestricted,narrow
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
    - hydra.sweep.dir=results/v1/study/physics_transfer/benchmarks
    - hydra.launcher.n_jobs=2
    - hydra.mode=MULTIRUN
    task:
    - +study=benchmarks
    - task.perception=full
    - task.physics=rcss,pymunk
    - progress=false
  job:
    name: sweep
    chdir: null
    override_dirname: +study=benchmarks,progress=false,task.perception=full,task.physics=rcss,pymunk
    id: ???
    num: ???
    config_name: eval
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
    cwd: /tmp/sweepwt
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
      study: benchmarks
      algorithm: handcoded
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
  name: handcoded
  hold_distance: 5.0
  dist_weight: 4.0
  hold_score: 90.0
episodes: 10000
fields: null
seed: 0
out: null
run: null
physics: null
progress: false
native: true
