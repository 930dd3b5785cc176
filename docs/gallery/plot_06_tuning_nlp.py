"""
A tuning NLP
============

Damp the shaft mode of a two-inertia drive by a speed-difference feedback gain ``K`` (an
active damper, N m s/rad): the smallest ``K`` whose closed loop has a damping ratio of at least
0.3, solved by IPOPT through CasADi, then checked by the eigenvalues of the tuned model.
"""

import casadi as ca
import matplotlib.pyplot as plt
import numpy as np

J1, J2, c, zeta_min = 0.01, 0.05, 400.0, 0.3


def A(K):
    """States (twist, w1, w2); the damper acts between the inertias with gain K."""
    return ca.vertcat(
        ca.horzcat(0, -1, 1),
        ca.horzcat(c / J1, -K / J1, K / J1),
        ca.horzcat(-c / J2, K / J2, -K / J2),
    )


K = ca.MX.sym("K")
w2 = c * (1 / J1 + 1 / J2)  # undamped mode squared: the characteristic polynomial s (s² + 2ζω s + ω²)
two_zeta_omega = K * (1 / J1 + 1 / J2)
nlp = {"x": K, "f": K**2, "g": two_zeta_omega - 2 * zeta_min * ca.sqrt(w2)}
solver = ca.nlpsol("tune", "ipopt", nlp, {"ipopt.print_level": 0, "print_time": 0})
sol = solver(x0=0.1, lbx=0.0, ubx=100.0, lbg=0.0, ubg=np.inf)
K_opt = float(sol["x"])
eig = np.linalg.eigvals(np.array(ca.evalf(A(K_opt))))
osc = eig[np.argmax(np.abs(eig.imag))]
zeta = -osc.real / abs(osc)
print(f"IPOPT: {solver.stats()['return_status']}, K = {K_opt:.4f} N m s/rad, damping ratio {zeta:.4f}")

Ks = np.linspace(0.0, 2 * K_opt, 50)
zetas = []
for k in Ks:
    e = np.linalg.eigvals(np.array(ca.evalf(A(k))))
    o = e[np.argmax(np.abs(e.imag))]
    zetas.append(-o.real / abs(o) if abs(o.imag) > 0 else 1.0)
fig, ax = plt.subplots(figsize=(7, 3.5))
ax.plot(Ks, zetas)
ax.axhline(zeta_min, ls="--", color="k", label="required")
ax.axvline(K_opt, ls=":", color="r", label=f"IPOPT: K = {K_opt:.3f}")
ax.set_xlabel("gain K in N m s/rad")
ax.set_ylabel("damping ratio of the shaft mode")
ax.legend()

plt.show()
