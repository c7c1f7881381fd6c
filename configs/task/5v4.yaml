# 5v4 on 35x35 (spec §3.1)
defaults:
  - task_schema
  - _self_

keepers: 5
takers: 4
length: 35
width: 35
# every other task field has TaskSpec's default (keepaway_bench/task.py, which documents each;
# keepaway-bench eval --help lists them): override any on the command line, e.g. task.perception=full
