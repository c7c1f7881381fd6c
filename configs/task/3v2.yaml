# 3v2 on 20x20 (spec §3.1)
defaults:
  - task_schema
  - _self_

keepers: 3
takers: 2
length: 20
width: 20
# every other task field has TaskSpec's default (keepaway_bench/task.py, which documents each;
# keepaway-bench eval --help lists them): override any on the command line, e.g. task.perception=full
