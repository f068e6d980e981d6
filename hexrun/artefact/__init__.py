"""The stable-configuration cache artefact: schema, reader, and the loaded cache object."""
