"""advdex-train: train the domain-adversarial VLM-DiT policy (JAAS action chunks, DiT action expert with AdaLN-Zero,
gradient-reversal domain discriminator) on mixtures of JAAS stores; see docs/advdex-train.md."""
