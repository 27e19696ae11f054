"""The paper's 2-DOF arm written out by hand, independently of Pinocchio.

Planar arm in the x-z plane, both joints about -y, gravity -z, angles from +x:
x = L1 c1 + L2 c12, z = L1 s1 + L2 s12.  Standard Lagrangian dynamics.
"""

import numpy as np

m1, m2 = 8.3, 5.0
L1, L2 = 0.45, 0.30
lc1, lc2 = 0.27, 0.28
I1, I2 = 0.025, 0.008
g0 = 9.81


def fk(q, l1=L1, l2=L2):
    q1, q2 = q
    return np.array([l1 * np.cos(q1) + l2 * np.cos(q1 + q2), l1 * np.sin(q1) + l2 * np.sin(q1 + q2)])


def jac(q, l1=L1, l2=L2):
    q1, q2 = q
    s1, c1, s12, c12 = np.sin(q1), np.cos(q1), np.sin(q1 + q2), np.cos(q1 + q2)
    return np.array([[-l1 * s1 - l2 * s12, -l2 * s12], [l1 * c1 + l2 * c12, l2 * c12]])


def jdot_qdot(q, v):
    q1, q2 = q
    w1, w12 = v[0], v[0] + v[1]
    return np.array([
        -L1 * np.cos(q1) * w1**2 - L2 * np.cos(q1 + q2) * w12**2,
        -L1 * np.sin(q1) * w1**2 - L2 * np.sin(q1 + q2) * w12**2,
    ])


def mass(q):
    c2 = np.cos(q[1])
    h11 = m1 * lc1**2 + I1 + m2 * (L1**2 + lc2**2 + 2 * L1 * lc2 * c2) + I2
    h12 = m2 * (lc2**2 + L1 * lc2 * c2) + I2
    h22 = m2 * lc2**2 + I2
    return np.array([[h11, h12], [h12, h22]])


def coriolis(q, v):
    h = m2 * L1 * lc2 * np.sin(q[1])
    return np.array([-h * (2 * v[0] * v[1] + v[1] ** 2), h * v[0] ** 2])


def gravity(q):
    q1, q2 = q
    return np.array([
        (m1 * lc1 + m2 * L1) * g0 * np.cos(q1) + m2 * lc2 * g0 * np.cos(q1 + q2),
        m2 * lc2 * g0 * np.cos(q1 + q2),
    ])
