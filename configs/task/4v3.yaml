# 4v3 on 30x30 (spec §3.1)
defaults:
  - task_schema
  - _self_

keepers: 4
takers: 3
length: 30
width: 30
profile: modern        # modern (rcssserver 19.0.0; the validated default) | classic (9.4.5 era, the paper-era profile, not validated), spec §4.1
perception: unrestricted  # unrestricted (360-degree noisy vision) | narrow (90-degree cone) | full (exact), spec §7.1
turnover_cycles: 4
possession_radius: 1.085
max_episode_cycles: 0  # 0 = no truncation (§3.2)
soccer_artifacts: true
controlled_ball_stops: null  # project rule for full perception, README "Fidelity": null the version's own (on in 0, off in 1) | true | false
communication: true    # noisy modes: one message per player per cycle (§7.6)
see_phase: random      # random | aligned (every player sees on the same 2 of 3 cycles), §7.2
version: 1             # dynamics: 1 the real server's where measured, the validated default with profile modern (the -v1 env ids; docs/fidelity.md; may change until issue 16 closes) | 0 the spec's pre-validation dynamics of every result before issue 16 (the -v0 env ids, with profile classic)
