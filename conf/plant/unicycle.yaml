# Eq. (1): the unicycle kinematics (states x, y, psi; inputs v, omega); its inner loop is the identity.
name: unicycle
