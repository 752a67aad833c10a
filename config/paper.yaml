# The paper's experiment (Section 4.1): 24 features, no irrelevant ones.
# ROS 2 parameter file: `--ros-args --params-file config/paper.yaml` for the
# nodes; the in-process commands read the same file with `--params-file`.
/**:
  ros__parameters:
    algorithm: pv
    seed: 0
    # task
    n_irrelevant: 0
    irrelevant_rate: 0.5
    reset_every: 200
    # partial-view learner (gamma, beta, eta, delta, tau, mu, lambda)
    gamma: 0.9
    beta: 0.99
    eta: 10
    delta: 10.0
    tau: 3
    mu: 124
    lam: 0.95
    generate_views: true
    # Q-learning baseline
    q_alpha: 0.1
    q_epsilon: 0.1
    # hand-coded gait: probability of a random command (0: the pure rule)
    handcoded_exploration: 0.0
