# keepaway-0.6 HandCodedAgent::handCoded, spec §11 (defaults of A.4)
name: handcoded
hold_distance: 5.0   # hold while the nearest taker is farther than this (m)
dist_weight: 4.0     # score = dist_weight * minD(Ki) + minA(Ki)
hold_score: 90.0     # pass only to a teammate whose score is strictly above this
