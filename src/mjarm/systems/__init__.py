"""One module per system: parameters, model builder, experiments (see mjarm.registry)."""
