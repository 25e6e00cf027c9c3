"""PADL stage 2: PPO with a joint skill discriminator."""
