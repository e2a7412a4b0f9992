"""SymPy derivations of the four-point form-closure quantities (Cornellà & Suárez).

Each module derives one topic and exposes ``kernels()``, a list of
:class:`derivation.codegen.Kernel` that ``derivation.generate`` renders into ``generated/``.
"""
