# 4v3 on 30x30 (spec §3.1)
defaults:
  - task_schema
  - _self_

keepers: 4
takers: 3
length: 30
width: 30
# every other task field has TaskSpec's default (keepaway_bench/task.py, which documents each;
# keepaway-bench eval --help lists them): override any on the command line, e.g. task.perception=full
