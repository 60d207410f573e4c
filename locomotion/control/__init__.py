"""The locomotion controller: state machine as data (machine), clip bank, playback, transitions,
motion connection, steering, the Controller itself and scripted simulation.

`from locomotion import Controller, Input` (lazy) or `from locomotion.control.controller
import Controller, Input, WorldPose`.
"""
