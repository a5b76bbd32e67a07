"""Learning (paper IV-V): the autoencoder, the neural map, trajectory bundles, the learned model."""
