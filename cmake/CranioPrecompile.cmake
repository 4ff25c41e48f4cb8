# Precompiled headers: the heavy third-party headers a target's files all include (gtest,
# Eigen, nlohmann/json, Beast) are parsed once per target instead of once per file. A cold
# build on CI's two cores is most of its time; this is where it went (docs/BENCHMARKS.md).
option(CRANIO_PCH "Precompile the common third-party headers of each target" ON)

set(CRANIO_PCH_COMMON <Eigen/Geometry> <nlohmann/json.hpp> <algorithm> <array> <chrono>
    <cmath> <cstdint> <filesystem> <functional> <map> <memory> <mutex> <optional> <string>
    <string_view> <thread> <vector>)
set(CRANIO_PCH_BEAST <boost/asio/io_context.hpp> <boost/asio/ip/tcp.hpp>
    <boost/asio/steady_timer.hpp> <boost/asio/strand.hpp> <boost/beast/core.hpp>
    <boost/beast/http.hpp> <boost/beast/websocket.hpp>)

# cranio_precompile(target [GTEST] [BEAST] [HEADERS <h>...])
function(cranio_precompile target)
  if(NOT CRANIO_PCH)
    return()
  endif()
  cmake_parse_arguments(PCH "GTEST;BEAST" "" "HEADERS" ${ARGN})
  set(headers ${CRANIO_PCH_COMMON} ${PCH_HEADERS})
  if(PCH_GTEST)
    list(APPEND headers <gtest/gtest.h>)
  endif()
  if(PCH_BEAST)
    list(APPEND headers ${CRANIO_PCH_BEAST})
  endif()
  target_precompile_headers(${target} PRIVATE ${headers})
endfunction()
