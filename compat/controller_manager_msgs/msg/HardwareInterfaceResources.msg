# One hardware interface a controller claims and the joints (resources) it claims on it.
string hardware_interface
string[] resources
