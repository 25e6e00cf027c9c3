"""Tasks (facing, location, strike): goal features and pure batched reward functions."""
