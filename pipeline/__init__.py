"""Scale-out layer (Ray actors, shards, training, tracking) built on :mod:`rex`."""
