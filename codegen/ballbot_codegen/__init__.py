"""Symbolic derivation of the ballbot models and the Rust emitter."""
