"""Evidence of alignment (the paper's H3): encode a checkpoint's human and robot latents, measure
their distance (raw and scale-free W2), kNN embodiment mixing and pseudo-pair agreement, and draw
t-SNE, nearest-neighbour and pseudo-pair figures. ``report.analyze`` is ``lerobot-egobridge analyze``."""
