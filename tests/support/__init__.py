"""Test support code: a DYNAMIXEL Protocol 2.0 servo emulator on a pseudo-terminal."""
