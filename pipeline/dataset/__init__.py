"""Datasets: their configs, the samples of a shard, the shard files, cards and progress, made on Ray."""
