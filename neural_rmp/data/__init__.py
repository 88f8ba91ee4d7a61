"""Expert rollouts as HDF5 shards, and the torch Dataset that labels them with the expert."""
