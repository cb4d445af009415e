# Training of the DEMOS networks and of the pose prior (python -m demos_ros.core.train),
# demos_ros.core.train.config.TrainConfig.  Comments: meaning (source).
train:
  num_threads: 1          # torch threads per process (1: the machine's cores are shared)
  device: auto            # auto (cuda when present, else cpu), cpu or cuda
  goalnet:
    optimizer: adam       # Adam (paper §4.1)
    lr: 1.0e-3            # step size (paper §4.1: 1e-3)
    weight_decay: 0.0     # L2 on the weights (paper: none stated)
    epochs: 20            # passes over the training samples (paper §4.1: 20)
    batch_size: 32        # samples per step and process (paper: not stated)
    seed: 0               # init, shuffling and sampling noise
    checkpoint_every: 1   # epochs between resumable checkpoints
    num_workers: 0        # DataLoader worker processes per training process
    store_fp16: false     # NAME.pt with float16 weights (half the size)
  routenet:
    optimizer: adam       # Adam (paper §4.1)
    lr: 1.0e-3            # step size (paper §4.1: 1e-3)
    weight_decay: 0.0
    epochs: 20            # paper §4.1: 20
    batch_size: 32
    seed: 0
    checkpoint_every: 1
    num_workers: 0
    store_fp16: false
  posenet:
    optimizer: adam       # Adam (paper §4.1)
    lr: 1.0e-3            # step size (paper §4.1: 3e-6, which leaves L_pose flat here: README "Training")
    weight_decay: 0.0
    epochs: 20            # paper §4.1: 20
    batch_size: 32
    seed: 0
    checkpoint_every: 1
    num_workers: 0
    store_fp16: false
  prior:                  # the VPoser-architecture pose prior (demos_ros.core.body.prior.PriorTrainConfig)
    epochs: 100           # passes over the pose set (20 leaves the generated poses' test MPJPE at 19 mm, 100 at 6 mm)
    batch_size: 256       # poses per Adam step and process
    lr: 1.0e-3            # Adam step size (VPoser v2: 1e-3)
    weight_decay: 1.0e-5  # L2 on the weights
    kl_weight: 5.0e-4     # weight of KL(q || N(0, I)) (VPoser v2 V02_05: 0.005, which doubles the error here)
    matrot_weight: 1.0    # chordal (Frobenius) rotation-matrix error
    geodesic_weight: 1.0  # mean geodesic angle (rad)
    num_neurons: 512      # hidden width (VPoser v2: 512)
    latent_dim: 32        # theta_p size (paper §3.1: 32)
    dropout: 0.1          # as VPoser v2
    seed: 0               # torch seed for init, shuffling and sampling
    checkpoint_every: 5   # epochs between resumable checkpoints
