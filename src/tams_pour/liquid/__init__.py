"""The liquid: the model of a pouring bottle and its compiled kernels."""
