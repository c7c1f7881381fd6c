hydra:
  run:
    dir: outputs/${now:%Y-%m-%d}/${now:%H-%M-%S}
  sweep:
    dir: results/v1/study/physics_transfer/frozen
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
      run: results/v1/study/physics_transfer/train/0,results/v1/study/physics_transfer/train/1,results/v1/study/physics_transfer/train/2,results/v1/study/physics_transfer/train/3,results/v1/study/physics_transfer/train/4,results/v1/study/physics_transfer/train/5,results/v1/study/physics_transfer/train/6,results/v1/study/physics_transfer/train/7,results/v1/study/physics_transfer/train/8,results/v1/study/physics_transfer/train/9,results/v1/study/physics_transfer/train/10,results/v1/study/physics_transfer/train/11,results/v1/study/physics_transfer/train/12,results/v1/study/physics_transfer/train/13,results/v1/study/physics_transfer/train/14,results/v1/study/physics_transfer/train/15,results/v1/study/physics_transfer/train/16,results/v1/study/physics_transfer/train/17,results/v1/study/physics_transfer/train/18,results/v1/study/physics_transfer/train/19
      physics: rcss,pymunk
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
    - hydra.sweep.dir=results/v1/study/physics_transfer/frozen
    - hydra.launcher.n_jobs=2
    - hydra.mode=MULTIRUN
    task:
    - +study=physics_transfer_eval
    - progress=false
  job:
    name: sweep
    chdir: null
    override_dirname: +study=physics_transfer_eval,progress=false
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
      study: physics_transfer_eval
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
  perception: unrestricted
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
episodes: 1000
fields: null
seed: 0
out: null
run: null
physics: null
progress: false
native: true
