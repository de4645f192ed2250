"""The world and how each method models it: physical shapes (`.world`), obstacle models and
their named constructions (`.obstacles`), the paper's cases (`.case`) and the
benchmark's scenario sets, generator and shortest path L* (`.scenarios`)."""
