"""phasefield-vesicle: phase-field and sharp-interface simulations of lipid vesicles.

BLAS runs single-threaded unless the user says otherwise: the vectors here are long and
the products small, and on 2 cores OpenBLAS's spinning threads made a 1-D dot product
of 1e5 numbers 200 times slower (8 ms instead of 0.04 ms) whenever another process held
the second core. Set OPENBLAS_NUM_THREADS before the first import of numpy to change it.
"""

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
