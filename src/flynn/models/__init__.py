"""The four policies: FLYNN and SmallWorldNet (connectome RNNs), EfficientNet-B0 and
MobileNetV3-large with a GRU; one interface for all of them."""
