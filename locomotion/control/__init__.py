"""The locomotion controller: the state machine as data (machine), the shared clip store, the
per-character crowd state, blend-space sources, motion connection, the Crowd that steps N
characters as arrays, the Controller (a crowd of one) and scripted simulation.

`from locomotion import Controller, Crowd, Input` (lazy) or
`from locomotion.control.controller import Controller, Input, WorldPose`.
"""
