"""The Robotiq 3-finger gripper's registers as the adapter and the simulated gripper read them."""
from types import SimpleNamespace

import pytest

from tams_pour.cell.robotiq_3f import CLOSED, OUTPUTS, command, reset, status_of


def registers(**values):
    names = ('gACT gMOD gGTO gIMC gSTA gDTA gDTB gDTC gDTS gFLT gPRA gPOA gCUA gPRB gPOB gCUB '
             'gPRC gPOC gCUC gPRS gPOS gCUS').split()
    return SimpleNamespace(**{**dict.fromkeys(names, 0), **values})


def test_a_close_command_activates_goes_and_asks_for_closed():
    close = command(True, speed=200, force=100)
    assert set(close) == set(OUTPUTS) and set(reset().values()) == {0}
    assert (close['rACT'], close['rGTO'], close['rPRA'], close['rSPA'], close['rFRA']) == (
        1, 1, CLOSED, 200, 100)
    with pytest.raises(ValueError, match='a register is 0..255'):
        command(True, force=300)


def test_the_status_says_activated_held_and_the_fault():
    moving = status_of(registers(gACT=1, gIMC=3, gGTO=1, gSTA=0, gPRA=255))
    assert moving.activated and moving.moving and not moving.done(255)
    held = status_of(registers(gACT=1, gIMC=3, gGTO=1, gSTA=2, gPRA=255, gDTA=2, gDTB=2,
                               gDTC=2))
    assert held.on_object and held.done(255) and not held.done(0)
    activating = status_of(registers(gACT=1, gIMC=1, gFLT=0x05))
    assert activating.activating and not activating.activated
    assert 'activation' in activating.fault
    assert status_of(registers(gFLT=0x42)).fault == 'fault code 0x42'
