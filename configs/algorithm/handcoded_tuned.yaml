# The hand-coded keepers (spec §11) with parameters chosen per configuration by the project's tuning sweep
# ("hand-coded, tuned by keepaway-bench sweep"). Each line is the `selected` of a tune folder under
# results/tuning/, made by the command in results/tuning/README.md; `keepaway-bench tune` prints the line.
name: handcoded_tuned
params: {}
