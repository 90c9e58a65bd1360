/* magctl.h: magnetic attitude control with two coil pairs (body X and Z):
 * the detumbling laws and the mapping of a wanted torque or dipole onto the
 * coils (docs/control.md, "The satellite law"). Units: tesla, A m^2, N m,
 * rad/s. Every output is finite; a field too weak to use gives zero. */
#ifndef MAGCTL_H
#define MAGCTL_H

#include <stdint.h>

#include "control/vec3.h"

/* Below this |B| (1 uT; the field in low orbit is 18 to 60 uT) a law has no
 * field to work with and commands nothing. */
#define MAGCTL_MIN_FIELD_T 1.0e-6f

/* The cross-product law m = k (w x B) / |B|^2 (A m^2). With the torque
 * m x B it is -k w_perp: the rate across the field decays with time
 * constant I / k. */
void magctl_cross_product(const vec3 *rate, const vec3 *field, float k, vec3 *m);
/* B-dot from two field samples dt_s apart: m = -k (B1 - B0) / (dt |B1|^2),
 * the cross-product law with the measured dB/dt = -w x B in place of
 * w x B (and of the gyros). */
void magctl_bdot(const vec3 *b0, const vec3 *b1, float dt_s, float k, vec3 *m);
/* The X and Z dipoles (m[0], m[2]; m[1] = 0) whose torque m x B comes
 * closest to the wanted torque (least squares over the two coils,
 * Tikhonov-regularised by reg |B|^2 on the normal matrix, so that a field near the XZ plane,
 * where only a torque about Y is possible, gives a bounded answer). The
 * torque along B is never reachable; this gives the rest as far as two
 * coils can. */
void magctl_torque_to_dipole(const vec3 *torque, const vec3 *field, float reg, vec3 *m);
/* A dipole's X and Z components as signed coil duties in 1/32767 units of
 * m_max each, both scaled down together when one would pass full duty (the
 * direction kept); its Y component is dropped (no coil there). */
void magctl_coil_duty(const vec3 *m, float m_max, int16_t duty_q15[2]);

#endif
