# Training of the project's own VPoser-architecture pose prior (theta_p in R^32),
# demos_ros.core.body.prior.train_prior / PriorTrainConfig. Comments: meaning (source).
prior:
  epochs: 20            # passes over the pose set
  batch_size: 256       # poses per Adam step
  lr: 1.0e-3            # Adam step size (VPoser v2: 1e-3)
  weight_decay: 1.0e-5  # L2 on the weights
  kl_weight: 5.0e-3     # weight of KL(q || N(0, I)) (VPoser v2 V02_05: 0.005)
  matrot_weight: 1.0    # chordal (Frobenius) rotation-matrix error
  geodesic_weight: 1.0  # mean geodesic angle (rad)
  num_neurons: 512      # hidden width (VPoser v2: 512)
  latent_dim: 32        # theta_p size (paper §3.1: 32)
  dropout: 0.1          # as VPoser v2
  seed: 0               # torch seed for init, shuffling and sampling
