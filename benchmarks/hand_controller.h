/*
 * The paper's controller written by hand (hand_controller.c): its interface.
 * hand_real is double, or float with -DHAND_FLOAT; time is double.
 */
#ifndef HAND_CONTROLLER_H
#define HAND_CONTROLLER_H

#ifdef HAND_FLOAT
typedef float hand_real;
#else
typedef double hand_real;
#endif

typedef struct {
    hand_real a_hat;
    hand_real k_hat[3];
} hand_state;

/* a_hat and k_hat at (26) */
void hand_init(hand_state *s);
/* the command at t from x = [x1, x2], then the estimates one period later */
void hand_step(hand_state *s, double t, const hand_real x[], hand_real u[]);

#endif
