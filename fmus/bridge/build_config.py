"""What the builder chooses for one Bridge FMU: its number of contact points and its
model identifier (``cbv_cosim.system.bridge_model``).

These are ``Bridge.fmu``'s, the one-contact bridge of CONTRACT.md, and what the
physics folder gives when imported directly. A ``Bridge_K<K>.fmu`` bundles another
copy of this module, written by ``cbv_cosim.fmu_build.builder``.
"""

N_CONTACTS = 1
MODEL_IDENTIFIER = "Bridge"
