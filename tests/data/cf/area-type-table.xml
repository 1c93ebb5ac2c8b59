<?xml version="1.0"?>
<area_type_table>
   <version_number>0</version_number>
   <date>2026-12-19</date>
</area_type_table>
