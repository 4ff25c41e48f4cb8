# The FRI client (protocol logic, codec, UDP link) as a library the plugin and its tests share.
find_package(Protobuf 3.21 REQUIRED)
protobuf_generate_cpp(FRI_PROTO_SRCS FRI_PROTO_HDRS fri.proto)
add_library(cranio_fri STATIC ${FRI_PROTO_SRCS} fri_codec.cc fri_client.cc fri_link.cc)
set_target_properties(cranio_fri PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_include_directories(cranio_fri PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR})
target_include_directories(cranio_fri SYSTEM PUBLIC ${Protobuf_INCLUDE_DIRS})
target_link_libraries(cranio_fri PUBLIC ${Protobuf_LIBRARIES} Eigen3::Eigen Threads::Threads)
# Warnings for our files; the generated ones are protoc's.
set_source_files_properties(fri_codec.cc fri_client.cc fri_link.cc PROPERTIES
  COMPILE_OPTIONS "${CRANIO_WARNINGS}")
