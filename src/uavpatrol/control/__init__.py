"""Patrol control: candidates, user instructions, safety, the patrol state machine. Pure, no I/O."""
