"""The connectome stage: FlyWire download, synthetic FAFB-format generator, preparation."""
