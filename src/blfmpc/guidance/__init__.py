"""From the models of the world to a command: the guidance field (`.field`, Eqs. 3-4 and
11-13), local-minimum remedies (`.escape`), the heading MPC (`.mpc`, Eqs. 5-9) and the
controllers with the speed law of Eq. 10 (`.controllers`)."""
