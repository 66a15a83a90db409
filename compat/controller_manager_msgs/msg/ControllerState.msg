# A loaded controller: its name, state ('running', 'stopped', 'initialized') and type.
string name
string state
string type
HardwareInterfaceResources[] claimed_resources
