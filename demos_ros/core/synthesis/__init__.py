"""Online DEMOS synthesis (paper §3.4): the latent motion buffer updated by the networks' hypotheses."""
