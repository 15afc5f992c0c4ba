"""Settings: typed, validated run settings parsed from a composed config, the optimizer options, composition, digest."""

from fpid.lazy import attributes

__all__ = ["CONFIG_DIR", "ControllerSettings", "FitnessSettings", "OptimizerSettings", "PlantSettings", "Settings",
           "SimSettings", "compose", "renamed_key", "settings_digest", "settings_record", "split_override"]
__getattr__ = attributes(__name__, {
    "CONFIG_DIR": "fpid.settings.location", "compose": "fpid.settings.compose",
    "ControllerSettings": "fpid.settings.sections", "PlantSettings": "fpid.settings.sections",
    "SimSettings": "fpid.settings.sections", "FitnessSettings": "fpid.settings.fitness",
    "OptimizerSettings": "fpid.settings.options", "Settings": "fpid.settings.settings",
    "renamed_key": "fpid.settings.renamed", "split_override": "fpid.settings.renamed",
    "settings_digest": "fpid.settings.digest", "settings_record": "fpid.settings.digest",
})
