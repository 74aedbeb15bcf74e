"""From one view to the object to grasp: the support and the objects in a scene, hypotheses of
the hidden side, and fusion of several views."""
