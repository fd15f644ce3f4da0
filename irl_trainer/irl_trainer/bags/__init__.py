"""rosbag2 MCAP bags (DESIGN.md section 6): writer, reader, QoS and schema helpers."""
from .metadata import BagInfo, MetadataError, TopicInfo
from .qos import QosError, parse_qos_yaml, qos_from_dict, qos_list, qos_to_dict, qos_yaml
from .reader import BagMessage, BagReader, ChannelInfo, is_bag
from .schemas import SchemaError, message_definition, type_hash
from .writer import BagError, BagWriter

__all__ = [
    "BagError", "BagInfo", "BagMessage", "BagReader", "BagWriter", "ChannelInfo",
    "MetadataError", "QosError", "SchemaError", "TopicInfo", "is_bag", "message_definition",
    "parse_qos_yaml", "qos_from_dict", "qos_list", "qos_to_dict", "qos_yaml", "type_hash",
]
