"""The policies: FLYNN, SmallWorldNet and the rewired fly (connectome RNNs), EfficientNet-B0
and MobileNetV3-large with a GRU; one interface for all of them."""
