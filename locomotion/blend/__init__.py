"""Motion interpolation: N-way log-map posture blending (nway), key-time synchronised playback
with root integration (interp), DTW time alignment (dtw) and feature-driven blend spaces
(blend_space: pseudo-inverse + RBF weights)."""
