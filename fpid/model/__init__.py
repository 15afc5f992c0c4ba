"""Model: the plant, the fuzzy layer, both closed-loop kernels and the reference metrics (numpy, scipy, numba only)."""

from fpid.lazy import attributes

__all__ = ["DiscretePlant", "KernelSettings", "closed_loop", "deviate", "discretise", "fast_metrics", "infer",
           "metrics"]
__getattr__ = attributes(__name__, {
    "DiscretePlant": "fpid.model.plant", "deviate": "fpid.model.plant", "discretise": "fpid.model.plant",
    "infer": "fpid.model.fuzzy", "KernelSettings": "fpid.model.kernel", "closed_loop": "fpid.model.kernel",
    "fast_metrics": "fpid.model.simd", "metrics": "fpid.model.metrics",
})
