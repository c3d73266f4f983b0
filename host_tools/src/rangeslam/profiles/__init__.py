"""Parameter profiles: the YAML <-> binary format, the profile link, push-profile / get-profile."""
