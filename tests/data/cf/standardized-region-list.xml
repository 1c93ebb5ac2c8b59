<?xml version="1.0"?>
<standardized_region_list>
   <version_number>0</version_number>
   <date>2026-12-19</date>
</standardized_region_list>
