"""AIP boxers: trainer package (character, motion data, environment, learning)."""
