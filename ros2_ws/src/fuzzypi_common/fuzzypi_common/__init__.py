"""What every fuzzypi package shares: the topic contract, stamps, frames, paths."""
