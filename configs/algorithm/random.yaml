# uniform over hold and the n - 1 passes, spec §11
name: random
