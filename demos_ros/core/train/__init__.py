"""Training of the DEMOS networks and the pose prior (no ROS).

``config`` (:class:`TrainConfig`, section ``train`` of ``config/train.yaml``),
``loop`` (the loop every network shares: seeds, progress, checkpoints and
resume, loss curves, DistributedDataParallel), ``distributed`` (the processes of
a ``torchrun`` run), ``prior`` (the pose prior on a dataset's poses) and
``cli`` (``python -m demos_ros.core.train <network> ...``).
"""
