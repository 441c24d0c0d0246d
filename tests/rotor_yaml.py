"""YAML text of small test rotors (a steel shaft, discs, isotropic bearings, lateral DOFs
only), shared by the linear-analysis tests."""
from __future__ import annotations


STEEL = "{E: 211.0e9, rho: 7810.0, nu: 0.3}"
ROSS_STEEL = "{E: 2.11e11, G: 8.12e10, nu: 0.29926108374384236, rho: 7810.0}"  # ross.materials.steel


def disc_rotor_yaml(name, length, n_el, diameter_mm, discs, bearings, steel=STEEL):
    """``discs``: [(node, mass, Ip, Id)], ``bearings``: [(node, k)]; nodes 1 … n_el + 1
    evenly spaced on [0, length] m; ux and rx held."""
    lines = [f"name: {name}",
             f"materials: {{steel: {steel}}}",
             "spools: {shaft: {speed_ratio: 1.0}}",
             "nodes:",
             f"  - line: {{first_id: 1, count: {n_el + 1}, start: [0, 0, 0], "
             f"end: [{length}, 0, 0]}}",
             "elements:",
             f"  - {{type: timoshenko_beam, chain: {{first: 1, last: {n_el + 1}}}, "
             f"material: steel, outer_diameter: {diameter_mm} mm, spool: shaft}}"]
    lines += [f"  - {{type: disc, node: {nd}, mass: {m}, Ip: {ip}, Id: {idd}, spool: shaft}}"
              for nd, m, ip, idd in discs]
    lines += [f"  - {{type: bearing, nodes: [{nd}], k: {k}}}" for nd, k in bearings]
    lines += ["constraints:",
              f"  - {{nodes: [{', '.join(str(i) for i in range(1, n_el + 2))}], "
              "dofs: [ux, rx]}"]
    return "\n".join(lines) + "\n"
