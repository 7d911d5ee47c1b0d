"""Control laws of Murray 1990 §3.4–3.6 as pure functions over (M, C, N, state, desired)."""
