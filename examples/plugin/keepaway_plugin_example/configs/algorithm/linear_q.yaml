# SMDP Q-learning with a linear function of the scaled state vector (examples/plugin)
name: linear_q
alpha: 0.1            # step size, divided by the number of features (state variables + bias); (0, 1]
epsilon: 0.05         # exploration: probability of a uniform action while learning; [0, 1]
distance_scale: 20.0  # metres; distances are divided by it (angles by 180) so features are about [0, 1]
