"""dasfa from Python in one page: a rigid core with a flexible boom built from
numpy arrays (no FE code needed), assembled, and its frequencies printed.

Run from a clone after `pip install ./crates/dasfa-py`:

    python examples/python_quickstart.py
"""

import numpy as np

import dasfa

# --- 1. The appendage: a 5 m cantilever boom, 10 lumped masses -------------
# Bending in y and z from the cantilever flexibility (point load P at x_j
# deflects x_i by P x_i^2 (3 x_j - x_i) / (6 EI) for x_i <= x_j), axial
# springs EA/dx in x. Nodal rotations are condensed out (no rotary inertia).
L, n, EI, EA, rho = 5.0, 10, 2.0e4, 1.0e7, 2.0  # m, -, N m^2, N, kg/m
x = np.linspace(0.0, L, n + 1)  # node 0 is the clamp
dx = L / n
m = np.full(n + 1, rho * dx)
m[-1] = m[0] = rho * dx / 2

xi = x[1:]
a, b = np.minimum.outer(xi, xi), np.maximum.outer(xi, xi)
K_bend = np.linalg.inv(a**2 * (3 * b - a) / (6 * EI))
K_axial = EA / dx * (2 * np.eye(n) - np.eye(n, k=1) - np.eye(n, k=-1))
K_axial[-1, -1] = EA / dx

# Fixed-interface modes per direction: K phi = w^2 diag(m) phi, mass-normalised.
freqs, shapes = [], []
for axis, K in [(0, K_axial), (1, K_bend), (2, K_bend)]:
    s = 1 / np.sqrt(m[1:])
    w2, v = np.linalg.eigh(s[:, None] * K * s[None, :])
    for k in range(n):
        mode = np.zeros((n + 1, 6))
        mode[1:, axis] = s * v[:, k]
        freqs.append(np.sqrt(w2[k]) / (2 * np.pi))
        shapes.append(mode)
order = np.argsort(freqs)
positions = np.column_stack([x, np.zeros(n + 1), np.zeros(n + 1)])

boom = dasfa.ModalData.from_arrays(
    positions,  # (n_nodes, 3), m
    m,  # (n_nodes,), kg
    np.array(shapes)[order],  # (n_modes, n_nodes, 6)
    np.array(freqs)[order],  # (n_modes,), Hz
    clamped=[1],  # node ids default to 1..n_nodes
    damping=np.full(3 * n, 0.005),
    name="boom",
)
f1 = 1.8751**2 / (2 * np.pi) * np.sqrt(EI / (rho * L**4))
print(f"boom: {boom.n_modes} cantilever modes, first {boom.frequencies_hz[0]:.4f} Hz "
      f"(continuous beam: {f1:.4f} Hz)")

inv = boom.invariants()  # about the clamp
print(f"      m = {inv.m:.3f} kg, s = {np.round(inv.s, 3)} kg m")
c = boom.completeness()
print(f"      completeness translation {np.round(c.translation, 6)}, rotation {np.round(c.rotation, 6)}")

# (A line of point masses has no inertia about its own axis: rotation x is 0 of 0.)

# --- 2. The spacecraft: a core and the boom on a hinge about z --------------
model = dasfa.Model.from_dict(
    {
        "model": {"name": "quickstart", "reference": "center_of_mass"},
        "core": {"mass": 500.0, "inertia": np.diag([120.0, 150.0, 100.0])},
        "appendage": [
            {
                "name": "boom",
                "modal": boom,
                "clamp_grid": 1,
                "attach": {"core": [0.6, 0.0, 0.0]},
                "hinge": {"axis": [0.0, 0.0, 1.0], "kind": "free", "angle_deg": 0.0},
                # Component-level truncation. Keep it: with every mode of a
                # lumped model the modes span the rigid hinge rotation too,
                # and M is singular.
                "modes": {"max_frequency_hz": 100.0},
            }
        ],
    }
)
kept = model.to_dict()["components"][0]["selection"]
print(f"\nkept {len(kept['kept'])} of {boom.n_modes} boom modes ({kept['criterion']})")
print(f"{model}: {model.n_dofs} coordinates, total mass {model.total_mass:.1f} kg")
print("  first coordinates:", model.dof_names[:8])

modes = model.system_modes()
flex = modes.frequencies_hz[modes.n_rigid :]
print(f"  {modes.n_rigid} rigid-body modes (6 + the free hinge); first flexible (Hz):", np.round(flex[:5], 4))

coeffs = model.coefficients("boom")
print("  I_s (kg m^2):\n", np.round(coeffs["I_s"], 3))
print("  F_tai shape:", coeffs["F_tai"].shape, " I_ai:", coeffs["I_ai"][0, 0].round(3), "kg m^2")

# --- 3. The boom turned by 30 degrees about its hinge ------------------------
turned = model.at_angles({"boom": 30.0}, degrees=True)
print("\nat 30 deg, first flexible (Hz):", np.round(turned.system_modes().frequencies_hz[7:12], 4))
